//! Reading the root file and everything it imports, each file once, imports first.

use super::Options;
use super::files::{Files, io_words, normalise};
use super::stdlib;
use crate::diag::{Code, Diagnostic, FileId, SourceMap, Span};
use crate::syntax::{self, ImportTarget, Item, Module};
use std::collections::HashMap;
use std::io;
use std::path::{Path, PathBuf};

/// One parsed source file.
pub struct Loaded {
    pub file: FileId,
    pub path: PathBuf,
    pub module: Module,
    pub root: bool,
}

impl Loaded {
    /// The folder that relative paths in this file are resolved against.
    pub fn dir(&self) -> PathBuf {
        self.path.parent().map(Path::to_path_buf).unwrap_or_default()
    }
}

pub struct Loader<'a> {
    pub files: &'a dyn Files,
    pub options: &'a Options,
    pub sources: SourceMap,
    pub loaded: Vec<Loaded>,
    pub diagnostics: Vec<Diagnostic>,
    /// Normalised path -> index in `loaded`, or `None` while its imports are being read.
    seen: HashMap<PathBuf, Option<usize>>,
}

/// Most files one spec may pull in through imports.
const MAX_MODULES: usize = 1000;

impl<'a> Loader<'a> {
    pub fn new(files: &'a dyn Files, options: &'a Options) -> Loader<'a> {
        Loader {
            files,
            options,
            sources: SourceMap::new(),
            loaded: Vec::new(),
            diagnostics: Vec::new(),
            seen: HashMap::new(),
        }
    }

    /// Loads `path` as the root. Returns its file id, or `None` when it cannot be read.
    pub fn load_root(&mut self, path: &Path) -> Option<FileId> {
        let path = normalise(path);
        match self.files.read(&path) {
            Ok(bytes) => Some(self.load_bytes(path, bytes, true, &mut Vec::new())),
            Err(e) => {
                self.diagnostics.push(
                    Diagnostic::error(
                        Code::ImportNotFound,
                        format!("cannot read `{}`: {}", path.display(), io_words(&e)),
                    )
                    .hint("check the path; specs are `.hnn` text files"),
                );
                None
            }
        }
    }

    /// Parses a file and, depth first, the files it imports. `chain` holds the files whose
    /// imports are being read, for cycle messages.
    fn load_bytes(&mut self, path: PathBuf, bytes: Vec<u8>, root: bool, chain: &mut Vec<PathBuf>) -> FileId {
        // What diagnostics show of the file: the text `parse_source`'s spans index.
        let file = self.sources.add(path.display().to_string(), syntax::source_text(&bytes));
        let (_, module) = syntax::parse_source(file, &bytes);
        self.seen.insert(path.clone(), None);
        chain.push(path.clone());
        let imports: Vec<(ImportTarget, Span)> = module
            .items
            .iter()
            .filter_map(|i| match i {
                Item::Import(imp) => Some((imp.target.clone(), imp.span)),
                _ => None,
            })
            .collect();
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        for (target, span) in imports {
            self.import(file, &dir, &target, span, chain);
        }
        chain.pop();
        self.seen.insert(path.clone(), Some(self.loaded.len()));
        self.loaded.push(Loaded { file, path, module, root });
        file
    }

    /// Reads a file: the embedded standard modules under `<std>/`, else through `files`.
    fn read(&self, path: &Path) -> io::Result<Vec<u8>> {
        if self.options.stdlib.is_none() && path.starts_with(stdlib::ROOT) {
            return stdlib::read(path)
                .map(|t| t.as_bytes().to_vec())
                .ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "no such file"));
        }
        self.files.read(path)
    }

    fn import(&mut self, from: FileId, dir: &Path, target: &ImportTarget, span: Span, chain: &mut Vec<PathBuf>) {
        let shown = match target {
            ImportTarget::Path(s) => format!("\"{}\"", s.value),
            ImportTarget::Std(parts) => {
                let name: Vec<&str> = parts.iter().map(|n| n.text.as_str()).collect();
                format!("std.{}", name.join("."))
            }
        };
        let candidates = self.options.import_candidates(dir, target);
        // The first candidate already loaded (or being loaded) or readable.
        let mut found = None;
        let mut first_error = None;
        for path in &candidates {
            if self.seen.contains_key(path) {
                found = Some((path.clone(), None));
                break;
            }
            match self.read(path) {
                Ok(bytes) => {
                    found = Some((path.clone(), Some(bytes)));
                    break;
                }
                Err(e) => {
                    first_error.get_or_insert(e);
                }
            }
        }
        let Some((path, bytes)) = found else {
            let why = first_error.map_or_else(|| "no such file".to_string(), |e| io_words(&e));
            let looked = candidates.first().map_or_else(String::new, |p| p.display().to_string());
            let d = Diagnostic::error(Code::ImportNotFound, format!("cannot import {shown}: {why}"))
                .at(from, span, format!("looked for `{looked}`"))
                .hint(self.not_found_hint(target, &candidates));
            self.diagnostics.push(d);
            return;
        };
        match self.seen.get(&path) {
            Some(Some(_)) => return,
            Some(None) => {
                let start = chain.iter().position(|p| *p == path).unwrap_or(0);
                let cycle: Vec<String> =
                    chain[start..].iter().chain([&path]).map(|p| p.display().to_string()).collect();
                self.diagnostics.push(
                    Diagnostic::error(Code::ImportCycle, format!("import cycle: {}", cycle.join(" -> ")))
                        .at(from, span, "this import closes the cycle")
                        .hint("move the shared items into a module that both files import"),
                );
                return;
            }
            None => {}
        }
        if self.loaded.len() + chain.len() >= MAX_MODULES {
            self.diagnostics.push(
                Diagnostic::error(Code::ImportNotFound, format!("more than {MAX_MODULES} imported files")).at(
                    from,
                    span,
                    "import not followed",
                ),
            );
            return;
        }
        if let Some(bytes) = bytes {
            self.load_bytes(path, bytes, false, chain);
        }
    }

    /// Where an import was looked for, and what there is.
    fn not_found_hint(&self, target: &ImportTarget, candidates: &[PathBuf]) -> String {
        match (target, &self.options.stdlib) {
            (ImportTarget::Std(_), Some(folder)) => {
                format!("standard modules are read from `{}` (HNN_STDLIB)", folder.display())
            }
            (ImportTarget::Std(_), None) => {
                let names: Vec<String> = stdlib::names_in("").iter().map(|n| format!("std.{n}")).collect();
                format!("the standard library has {}", names.join(", "))
            }
            (ImportTarget::Path(_), _) if candidates.len() > 1 => {
                let dirs: Vec<String> = self.options.lib_path.iter().map(|d| format!("`{}`", d.display())).collect();
                format!(
                    "paths are relative to the importing file, then to the --lib-path and HNNC_PATH folders ({})",
                    dirs.join(", ")
                )
            }
            (ImportTarget::Path(_), _) => "paths are relative to the importing file".to_string(),
        }
    }
}
