//! Where a session's files come from: the [`World`] trait (as typst's `World`), read by the
//! checker for missions, imports, includes and table data, and by the session for the stdlib's
//! data files (the coast field, the coastlines).
//!
//! [`FsWorld`] reads the disk and the stdlib embedded in the binary (or a directory,
//! `OCP_STDLIB`); [`MemoryWorld`] lays files held in memory over another world, as an editor
//! does with unsaved buffers and as tests do with generated missions. Owns reading bytes only:
//! turning a failed read into a diagnostic (E09xx) is the checker's.

mod stdlib;

pub use stdlib::StdlibSource;

use std::collections::HashMap;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Files larger than this are refused (spans are `u32` byte offsets; no mission is near it).
pub const MAX_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Why a file could not be read.
#[derive(Debug)]
pub enum ReadError {
    /// No file at that path.
    NotFound,
    /// The path names a directory.
    Directory,
    /// Larger than [`MAX_FILE_BYTES`]; the size in bytes.
    TooLarge(u64),
    /// Any other failure of the read.
    Io(io::Error),
}

/// The files a session can read. Paths are as the user wrote them (relative imports are
/// already joined to the importing file's folder); stdlib files are named by their path inside
/// `stdlib/` (`earth.ocp`, `data/p230.csv`).
pub trait World: Send + Sync {
    /// The bytes of a file.
    fn read(&self, path: &Path) -> Result<Vec<u8>, ReadError>;
    /// The bytes of a stdlib file, or `None` if the stdlib has no such file.
    fn stdlib(&self, relative: &str) -> Option<io::Result<Vec<u8>>>;
    /// The names of the stdlib's modules (for "did you mean").
    fn stdlib_modules(&self) -> Vec<String>;
    /// The names of the files in a folder (for "did you mean" when a file is missing); none
    /// by default.
    fn file_names(&self, _dir: &Path) -> Vec<String> {
        Vec::new()
    }
}

/// The disk, and the stdlib embedded in the binary or in a directory.
#[derive(Clone, Debug, Default)]
pub struct FsWorld {
    stdlib: StdlibSource,
}

impl FsWorld {
    /// Reads the stdlib from `stdlib`.
    pub fn new(stdlib: StdlibSource) -> FsWorld {
        FsWorld { stdlib }
    }

    /// The stdlib of the environment: the directory `OCP_STDLIB` if it is set and not empty,
    /// otherwise the embedded one.
    pub fn from_env() -> FsWorld {
        match std::env::var_os("OCP_STDLIB") {
            Some(dir) if !dir.is_empty() => FsWorld::new(StdlibSource::Dir(PathBuf::from(dir))),
            _ => FsWorld::default(),
        }
    }
}

impl World for FsWorld {
    fn read(&self, path: &Path) -> Result<Vec<u8>, ReadError> {
        let meta = std::fs::metadata(path).map_err(|_| ReadError::NotFound)?;
        if meta.is_dir() {
            return Err(ReadError::Directory);
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(ReadError::TooLarge(meta.len()));
        }
        std::fs::read(path).map_err(ReadError::Io)
    }

    fn file_names(&self, dir: &Path) -> Vec<String> {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        std::fs::read_dir(dir)
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| e.file_name().into_string().ok())
            .collect()
    }

    fn stdlib(&self, relative: &str) -> Option<io::Result<Vec<u8>>> {
        stdlib::read(&self.stdlib, relative)
    }

    fn stdlib_modules(&self) -> Vec<String> {
        stdlib::module_names(&self.stdlib)
    }
}

/// Files held in memory, laid over another world: a path in the overlay reads from memory,
/// every other path and the stdlib from the world below.
#[derive(Clone)]
pub struct MemoryWorld {
    files: HashMap<PathBuf, Vec<u8>>,
    below: Arc<dyn World>,
}

impl MemoryWorld {
    /// An empty overlay over `below`.
    pub fn over(below: impl World + 'static) -> MemoryWorld {
        MemoryWorld {
            files: HashMap::new(),
            below: Arc::new(below),
        }
    }

    /// Sets (or replaces) the text of the file at `path`.
    pub fn set(&mut self, path: impl Into<PathBuf>, text: impl Into<Vec<u8>>) {
        self.files.insert(path.into(), text.into());
    }
}

impl World for MemoryWorld {
    fn read(&self, path: &Path) -> Result<Vec<u8>, ReadError> {
        match self.files.get(path) {
            Some(bytes) if bytes.len() as u64 > MAX_FILE_BYTES => {
                Err(ReadError::TooLarge(bytes.len() as u64))
            }
            Some(bytes) => Ok(bytes.clone()),
            None => self.below.read(path),
        }
    }

    fn file_names(&self, dir: &Path) -> Vec<String> {
        let mut names = self.below.file_names(dir);
        names.extend(
            self.files
                .keys()
                .filter(|p| p.parent() == Some(dir))
                .filter_map(|p| p.file_name()?.to_str().map(str::to_string)),
        );
        names
    }

    fn stdlib(&self, relative: &str) -> Option<io::Result<Vec<u8>>> {
        self.below.stdlib(relative)
    }

    fn stdlib_modules(&self) -> Vec<String> {
        self.below.stdlib_modules()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_overlay_reads_its_own_files_first_and_the_world_below_for_the_rest() {
        let mut world = MemoryWorld::over(FsWorld::default());
        world.set("/nowhere/mission.ocp", "param x in [0, 1]");
        assert_eq!(
            world.read(Path::new("/nowhere/mission.ocp")).ok(),
            Some(b"param x in [0, 1]".to_vec())
        );
        assert!(matches!(
            world.read(Path::new("/nowhere/other.ocp")),
            Err(ReadError::NotFound)
        ));
        assert!(world.stdlib("earth.ocp").is_some_and(|r| r.is_ok()));
        assert!(world.stdlib_modules().iter().any(|m| m == "earth"));
    }

    #[test]
    fn a_directory_is_not_a_file() {
        let dir = std::env::temp_dir();
        assert!(matches!(
            FsWorld::default().read(&dir),
            Err(ReadError::Directory)
        ));
    }
}
