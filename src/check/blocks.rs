//! Names of verify blocks: `verify NAME: P on S` must be unique in its file (E0707), and
//! unnamed blocks of the same `P on S` are numbered (`P on S #2`) with a warning (W0004),
//! so that `--only`, the report and figure files can tell them apart.

use super::{At, Checker};
use crate::diag::{Code, Diagnostic};
use crate::syntax::{self as ast, Item};

impl Checker<'_> {
    /// The block's index among the unnamed blocks of its `P on S` in its file (1 for the
    /// first and for named blocks), after reporting a duplicate name or pair.
    pub(super) fn verify_index(&mut self, at: At<ast::Verify>) -> usize {
        let v = at.item;
        let earlier = at
            .loaded
            .module
            .items
            .iter()
            .take_while(|i| !matches!(i, Item::Verify(w) if std::ptr::eq(w, v)))
            .filter_map(|i| match i {
                Item::Verify(w) => Some(w),
                _ => None,
            });
        let pair = |w: &ast::Verify| w.planner.text == v.planner.text && w.scenario.text == v.scenario.text;
        match &v.name {
            Some(name) => {
                let first = earlier.filter_map(|w| w.name.as_ref()).find(|n| n.text == name.text);
                if let Some(first) = first {
                    self.push(
                        Diagnostic::error(
                            Code::DuplicateVerifyName,
                            format!("verify block `{}` is defined twice", name.text),
                        )
                        .at(at.file, name.span, "named again here")
                        .also(at.file, first.span, "first named here")
                        .hint("give each verify block its own name"),
                    );
                }
                1
            }
            None => {
                let index = 1 + earlier.filter(|w| w.name.is_none() && pair(w)).count();
                if index > 1 {
                    let what = format!("{} on {}", v.planner.text, v.scenario.text);
                    self.push(
                        Diagnostic::warning(
                            Code::UnnamedDuplicate,
                            format!("`{what}` is verified again without a name; this block is `{what} #{index}`"),
                        )
                        .at(at.file, v.span, format!("`{what} #{index}`"))
                        .hint(format!("name the blocks to tell them apart: `verify NAME: {what}`")),
                    );
                }
                index
            }
        }
    }
}
