//! Reading the root file and everything it imports, each file once, imports first.

use super::files::{Files, io_words, normalise};
use crate::diag::{Code, Diagnostic, FileId, SourceMap, Span};
use crate::syntax::{self, ImportTarget, Item, Module};
use std::collections::HashMap;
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
    pub stdlib: PathBuf,
    pub sources: SourceMap,
    pub loaded: Vec<Loaded>,
    pub diagnostics: Vec<Diagnostic>,
    /// Normalised path -> index in `loaded`, or `None` while its imports are being read.
    seen: HashMap<PathBuf, Option<usize>>,
}

/// Most files one spec may pull in through imports.
const MAX_MODULES: usize = 1000;

impl<'a> Loader<'a> {
    pub fn new(files: &'a dyn Files, stdlib: PathBuf) -> Loader<'a> {
        Loader {
            files,
            stdlib,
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

    fn import(&mut self, from: FileId, dir: &Path, target: &ImportTarget, span: Span, chain: &mut Vec<PathBuf>) {
        let (path, shown) = match target {
            ImportTarget::Path(s) => (normalise(&dir.join(&s.value)), format!("\"{}\"", s.value)),
            ImportTarget::Std(parts) => {
                let mut p = self.stdlib.clone();
                for part in parts {
                    p.push(&part.text);
                }
                p.set_extension("hnn");
                let name: Vec<&str> = parts.iter().map(|n| n.text.as_str()).collect();
                (normalise(&p), format!("std.{}", name.join(".")))
            }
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
        match self.files.read(&path) {
            Ok(bytes) => {
                self.load_bytes(path, bytes, false, chain);
            }
            Err(e) => {
                let mut d = Diagnostic::error(Code::ImportNotFound, format!("cannot import {shown}: {}", io_words(&e)))
                    .at(from, span, format!("looked for `{}`", path.display()));
                d = match target {
                    ImportTarget::Std(_) => d.hint(format!(
                        "standard modules live in `{}`; set HNN_STDLIB to use another folder",
                        self.stdlib.display()
                    )),
                    ImportTarget::Path(_) => d.hint("paths are relative to the importing file"),
                };
                self.diagnostics.push(d);
            }
        }
    }
}
