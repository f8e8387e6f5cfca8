//! File access for the checker, behind a trait so tests and the editor can pass
//! in-memory files (the checker itself does no IO).

use std::collections::HashMap;
use std::io;
use std::path::{Component, Path, PathBuf};

/// Where the checker reads source files, imported modules and network files from.
pub trait Files {
    /// The whole content of `path`.
    fn read(&self, path: &Path) -> io::Result<Vec<u8>>;
}

/// The real file system.
#[derive(Debug, Default, Clone, Copy)]
pub struct DiskFiles;

/// Largest file the checker reads (source or network), in bytes.
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;

impl Files for DiskFiles {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        let meta = std::fs::metadata(path)?;
        if meta.is_dir() {
            return Err(io::Error::new(io::ErrorKind::InvalidInput, "is a directory"));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!("file is {} bytes, over the {MAX_FILE_BYTES}-byte limit", meta.len()),
            ));
        }
        std::fs::read(path)
    }
}

/// Files held in memory, keyed by normalised path; for tests and unsaved editor buffers.
/// `fallback` (when set) is asked for paths not held here.
#[derive(Default)]
pub struct MemFiles<'a> {
    files: HashMap<PathBuf, Vec<u8>>,
    fallback: Option<&'a dyn Files>,
}

impl<'a> MemFiles<'a> {
    pub fn new() -> MemFiles<'a> {
        MemFiles::default()
    }

    /// Files in memory first, then `fallback` (e.g. the disk).
    pub fn over(fallback: &'a dyn Files) -> MemFiles<'a> {
        MemFiles { files: HashMap::new(), fallback: Some(fallback) }
    }

    pub fn insert(&mut self, path: impl AsRef<Path>, content: impl Into<Vec<u8>>) {
        self.files.insert(normalise(path.as_ref()), content.into());
    }
}

impl Files for MemFiles<'_> {
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        match self.files.get(&normalise(path)) {
            Some(c) => Ok(c.clone()),
            None => match self.fallback {
                Some(f) => f.read(path),
                None => Err(io::Error::new(io::ErrorKind::NotFound, "no such file")),
            },
        }
    }
}

/// An IO error in words for a diagnostic: "no such file" rather than
/// "No such file or directory (os error 2)".
pub fn io_words(e: &io::Error) -> String {
    match e.kind() {
        io::ErrorKind::NotFound => "no such file".to_string(),
        io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ => {
            let text = e.to_string();
            match text.find(" (os error") {
                Some(i) => text[..i].to_string(),
                None => text,
            }
        }
    }
}

/// `a/./b/../c` -> `a/c`, without touching the file system.
pub fn normalise(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.components().next_back() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir) => {}
                _ => out.push(".."),
            },
            other => out.push(other.as_os_str()),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_paths() {
        assert_eq!(normalise(Path::new("a/./b/../c.hnn")), PathBuf::from("a/c.hnn"));
        assert_eq!(normalise(Path::new("../x")), PathBuf::from("../x"));
        assert_eq!(normalise(Path::new("a/../../x")), PathBuf::from("../x"));
        assert_eq!(normalise(Path::new("/a/../../x")), PathBuf::from("/x"));
    }

    #[test]
    fn io_errors_in_words() {
        let e = io::Error::new(io::ErrorKind::NotFound, "x");
        assert_eq!(io_words(&e), "no such file");
        assert_eq!(io_words(&io::Error::from_raw_os_error(21)), "Is a directory");
    }

    #[test]
    fn memory_files_read_back() {
        let mut m = MemFiles::new();
        m.insert("specs/a.hnn", "system A {}");
        assert!(m.read(Path::new("specs/./a.hnn")).is_ok());
        assert!(m.read(Path::new("specs/b.hnn")).is_err());
    }
}
