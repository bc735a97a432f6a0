//! The standard library's files: embedded in the binary by `build.rs` (every file under
//! `stdlib/`, data included), or read from a directory given at run time (`OCP_STDLIB`).

use std::path::PathBuf;

include!(concat!(env!("OUT_DIR"), "/stdlib_files.rs"));

/// Where stdlib modules come from.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum StdlibSource {
    /// The files embedded at build time.
    #[default]
    Embedded,
    /// A directory on disk (the `OCP_STDLIB` override).
    Dir(PathBuf),
}

/// The bytes of a stdlib file given by its path inside `stdlib/` (`earth.ocp`,
/// `data/p230.csv`), or `None` if it does not exist.
pub fn read(source: &StdlibSource, relative: &str) -> Option<Result<Vec<u8>, std::io::Error>> {
    match source {
        StdlibSource::Embedded => STDLIB_FILES
            .iter()
            .find(|(name, _)| *name == relative)
            .map(|(_, bytes)| Ok(bytes.to_vec())),
        StdlibSource::Dir(dir) => {
            let path = dir.join(relative);
            if path.exists() {
                Some(std::fs::read(path))
            } else {
                None
            }
        }
    }
}

/// Names of the stdlib modules (for "did you mean").
pub fn module_names(source: &StdlibSource) -> Vec<String> {
    match source {
        StdlibSource::Embedded => STDLIB_FILES
            .iter()
            .filter_map(|(n, _)| n.strip_suffix(".ocp"))
            .filter(|n| !n.contains('/'))
            .map(str::to_string)
            .collect(),
        StdlibSource::Dir(dir) => std::fs::read_dir(dir)
            .map(|rd| {
                rd.filter_map(|e| e.ok())
                    .filter_map(|e| {
                        e.file_name()
                            .to_str()
                            .and_then(|n| n.strip_suffix(".ocp"))
                            .map(str::to_string)
                    })
                    .collect()
            })
            .unwrap_or_default(),
    }
}
