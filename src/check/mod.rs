//! The checker: syntax trees -> a checked [`Model`], with every error of every file.
//!
//! Invariant: pure. All file access goes through [`Files`], so tests and the editor pass
//! in-memory files. Every item is checked even when others fail; one run reports every
//! error, and the model holds what could be understood (partial results).

mod blocks;
pub mod bounds;
pub mod exact;
mod expr;
pub mod files;
mod load;
mod methods;
pub mod model;
mod names;
pub mod netfile;
mod network;
mod planner;
mod scenario;
mod sets;
pub mod stdlib;
mod system;
pub mod units;
mod verify;

pub use files::{DiskFiles, Files, MemFiles};
pub use model::Model;

use crate::diag::{Code, Diagnostic, FileId, SourceMap, Span};
use crate::syntax::{ImportTarget, Item};
use load::{Loaded, Loader};
use model::Origin;
use names::Global;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Settings of a check run.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// A folder that replaces the embedded standard modules (`HNN_STDLIB`, for hnnc's
    /// developers); `None`: the modules compiled into hnnc ([`stdlib`]).
    pub stdlib: Option<PathBuf>,
    /// Folders searched in order for an `import "FILE"` that is not beside the importing
    /// file (`--lib-path`, then `HNNC_PATH`).
    pub lib_path: Vec<PathBuf>,
}

impl Options {
    /// `HNN_STDLIB` and `HNNC_PATH` (colon-separated) from the environment.
    pub fn from_env() -> Options {
        let stdlib = std::env::var_os("HNN_STDLIB").filter(|s| !s.is_empty()).map(PathBuf::from);
        let lib_path = std::env::var_os("HNNC_PATH")
            .map(|v| std::env::split_paths(&v).filter(|p| !p.as_os_str().is_empty()).collect())
            .unwrap_or_default();
        Options { stdlib, lib_path }
    }

    /// The files an import may name, in search order (the first that exists is read):
    /// `std.a.b` is `a/b.hnn` of the standard library; a relative `"FILE"` is looked for
    /// beside the importing file (in `dir`), then in each [`Options::lib_path`] folder.
    pub fn import_candidates(&self, dir: &Path, target: &ImportTarget) -> Vec<PathBuf> {
        match target {
            ImportTarget::Std(parts) => {
                let parts: Vec<&str> = parts.iter().map(|n| n.text.as_str()).collect();
                vec![match &self.stdlib {
                    Some(folder) => {
                        let mut p = folder.clone();
                        parts.iter().for_each(|s| p.push(s));
                        p.set_extension("hnn");
                        files::normalise(&p)
                    }
                    None => stdlib::virtual_path(&parts),
                }]
            }
            ImportTarget::Path(s) => {
                let file = Path::new(&s.value);
                let mut out = vec![files::normalise(&dir.join(file))];
                if file.is_relative() {
                    out.extend(self.lib_path.iter().map(|d| files::normalise(&d.join(file))));
                }
                out
            }
        }
    }
}

/// The result of a check: the sources read, the model, and every diagnostic.
pub struct Checked {
    pub sources: SourceMap,
    pub model: Model,
    pub diagnostics: Vec<Diagnostic>,
    /// The root file, when it could be read.
    pub root: Option<FileId>,
}

impl Checked {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Checks the spec at `path` and everything it imports.
pub fn check_file(path: &Path, files: &dyn Files, options: &Options) -> Checked {
    let mut loader = Loader::new(files, options);
    let root = loader.load_root(path);
    let mut diagnostics = std::mem::take(&mut loader.diagnostics);
    for l in &mut loader.loaded {
        diagnostics.append(&mut l.module.diagnostics);
    }
    let mut checker = Checker {
        files,
        sources: &loader.sources,
        loaded: &loader.loaded,
        diags: diagnostics,
        globals: HashMap::new(),
        model: Model::default(),
        consts: HashMap::new(),
        net_files: HashMap::new(),
        broken: loader.loaded.iter().flat_map(|l| l.module.broken.iter().cloned()).collect(),
    };
    checker.run();
    let mut diagnostics = checker.diags;
    let model = checker.model;
    diagnostics.sort_by(|a, b| {
        let key = |d: &Diagnostic| d.primary.as_ref().map(|l| (l.file, l.span.start));
        key(a).cmp(&key(b))
    });
    diagnostics.dedup();
    Checked { sources: loader.sources, model, diagnostics, root }
}

/// State of one check run.
pub(crate) struct Checker<'a> {
    files: &'a dyn Files,
    sources: &'a SourceMap,
    loaded: &'a [Loaded],
    diags: Vec<Diagnostic>,
    globals: HashMap<String, Global>,
    model: Model,
    /// Constants by name: their value once folded.
    consts: HashMap<String, names::ConstState>,
    /// Network files already read, by resolved path.
    net_files: HashMap<PathBuf, network::NetRead>,
    /// Names of items that did not parse (already reported): never "unknown".
    broken: std::collections::HashSet<String>,
}

/// One item with the file it came from.
pub(crate) struct At<'m, T> {
    pub file: FileId,
    pub loaded: &'m Loaded,
    pub item: &'m T,
}

impl<T> Clone for At<'_, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for At<'_, T> {}

impl<'m, T> At<'m, T> {
    fn origin(&self, span: Span) -> Origin {
        Origin { file: self.file, span }
    }
}

impl<'a> Checker<'a> {
    fn push(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// Errors so far: an item is sound for planning when checking it added none.
    fn error_count(&self) -> usize {
        self.diags.iter().filter(|d| d.is_error()).count()
    }

    fn doc(&self, loaded: &Loaded, span: Span) -> Option<String> {
        loaded.module.doc_for(self.sources.text(loaded.file), span)
    }

    fn run(&mut self) {
        let decls = self.declare_globals();
        for name in &decls.consts {
            self.const_value(name);
        }
        for &(m, i) in &decls.systems {
            if let Some(Item::System(s)) = self.item(m, i) {
                self.check_system(self.at(m, s));
            }
        }
        for &(m, i) in &decls.networks {
            if let Some(Item::Network(n)) = self.item(m, i) {
                self.check_network(self.at(m, n));
            }
        }
        for &(m, i) in &decls.planners {
            if let Some(Item::Planner(p)) = self.item(m, i) {
                self.check_planner(self.at(m, p));
            }
        }
        for &(m, i) in &decls.scenarios {
            if let Some(Item::Scenario(s)) = self.item(m, i) {
                self.check_scenario(self.at(m, s));
            }
        }
        let loaded = self.loaded;
        for l in loaded {
            for item in &l.module.items {
                match item {
                    Item::Verify(v) => self.check_verify(At { file: l.file, loaded: l, item: v }),
                    Item::Train(t) => self.check_train(At { file: l.file, loaded: l, item: t }),
                    _ => {}
                }
            }
        }
        self.warn_unused_networks();
    }

    /// W0002: a network that no planner calls (its file is still read and checked). Only
    /// in a run without errors: a planner with errors may be the one that calls it.
    fn warn_unused_networks(&mut self) {
        if self.error_count() > 0 {
            return;
        }
        let mut used = vec![false; self.model.networks.len()];
        for p in &self.model.planners {
            p.control.clone().visit_nets(&mut |n| {
                if let Some(u) = used.get_mut(*n) {
                    *u = true;
                }
            });
        }
        let unused: Vec<(String, Origin)> = self
            .model
            .networks
            .iter()
            .zip(&used)
            .filter(|(n, u)| n.ok && !**u)
            .map(|(n, _)| (n.name.clone(), n.origin))
            .collect();
        for (name, o) in unused {
            self.push(
                Diagnostic::warning(Code::UnusedItem, format!("network `{name}` is declared but no planner calls it"))
                    .at(o.file, o.span, "never called")
                    .hint("call it from a planner, or remove the `network` item"),
            );
        }
    }

    fn item(&self, module: usize, index: usize) -> Option<&'a Item> {
        self.loaded.get(module)?.module.items.get(index)
    }

    fn at<T>(&self, module: usize, item: &'a T) -> At<'a, T> {
        let loaded = &self.loaded[module.min(self.loaded.len().saturating_sub(1))];
        At { file: loaded.file, loaded, item }
    }
}
