//! Rename: a declaration is found again in every open document's analysis by its file and
//! the offset of its name (indexes differ between analyses; those two do not), so files
//! that import the declaring one are renamed too.

use super::index::{Index, Target};
use super::position::LineIndex;
use crate::check::Checked;
use crate::diag::FileId;
use lsp_types::Range;

/// A declaration, as every analysis can name it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Key {
    pub file: String,
    pub start: usize,
    pub name: String,
}

pub fn key(checked: &Checked, index: &Index, def: usize) -> Option<Key> {
    let d = index.defs.get(def)?;
    Some(Key { file: checked.sources.name(d.file).to_string(), start: d.span.start, name: d.name.clone() })
}

/// Where the declaration and its uses are in `file`, by this analysis.
pub fn places(checked: &Checked, index: &Index, key: &Key, file: FileId) -> Vec<Range> {
    let same = |d: &super::index::Def| {
        d.span.start == key.start && d.name == key.name && checked.sources.name(d.file) == key.file
    };
    let Some(def) = index.defs.iter().position(same) else { return Vec::new() };
    let lines = LineIndex::new(checked.sources.text(file));
    let decl = index.defs.get(def).filter(|d| d.file == file).map(|d| d.span);
    let uses = index.refs.iter().filter(|r| r.file == file && matches!(r.target, Target::Def(t) if t == def));
    let mut out: Vec<Range> = Vec::new();
    for span in decl.into_iter().chain(uses.map(|r| r.span)) {
        let range = lines.range(span.start, span.end);
        if !out.contains(&range) {
            out.push(range);
        }
    }
    out
}
