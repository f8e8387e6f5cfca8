//! Syntax: source bytes -> syntax tree with byte spans. No meaning here: names are not
//! resolved and nothing is checked beyond the grammar.
//!
//! Invariant: never panics and never recurses without bound on any input. Nesting is
//! limited by `split` before pest runs; expression depth by the tree builder.

pub mod ast;
mod errors;
mod parser;
pub mod split;

use crate::diag::{Code, Diagnostic, FileId, Span};
pub use ast::*;
pub use split::DocComment;

/// Largest source file accepted, in bytes.
pub const MAX_SOURCE_BYTES: usize = 8 * 1024 * 1024;

/// Every keyword word of the grammar (reserved or contextual), for messages.
pub const KEYWORD_WORDS: &[&str] = &[
    "import",
    "const",
    "system",
    "state",
    "input",
    "param",
    "der",
    "network",
    "planner",
    "for",
    "every",
    "behavior",
    "otherwise",
    "argmax",
    "trigger",
    "mode",
    "scenario",
    "initial",
    "at",
    "unsafe",
    "goal",
    "reach",
    "horizon",
    "window",
    "over",
    "avoiding",
    "verify",
    "expect",
    "method",
    "partition",
    "train",
    "from",
    "on",
    "in",
    "if",
    "and",
    "or",
    "not",
    "format",
    "activation",
    "once",
    "update",
    "safe",
    "unknown",
    "no",
    "bernstein",
    "degree",
    "taylor",
    "order",
    "interval",
    "auto",
    "samples",
    "time",
    "limit",
    "hidden",
    "output",
    "seed",
    "epochs",
];

/// A parsed source file: every item that parsed, its doc comments, and what went wrong.
#[derive(Debug, Clone)]
pub struct Module {
    pub file: FileId,
    pub items: Vec<Item>,
    pub docs: Vec<DocComment>,
    pub diagnostics: Vec<Diagnostic>,
    /// Names of items that failed to parse: the checker does not call them unknown.
    pub broken: Vec<String>,
}

impl Module {
    /// The doc comment of the declaration at `span`: `///` lines right before it, or a
    /// `///` comment after it on the same line.
    pub fn doc_for(&self, text: &str, span: Span) -> Option<String> {
        let mut lines: Vec<&str> = Vec::new();
        let mut cursor = span.start;
        for d in self
            .docs
            .iter()
            .rev()
            .filter(|d| !d.trailing && d.span.end <= span.start)
        {
            let between = text.get(d.span.end..cursor).unwrap_or("x");
            if !between.trim().is_empty() {
                break;
            }
            lines.push(&d.text);
            cursor = d.span.start;
        }
        if lines.is_empty() {
            let line_end = text[span.start.min(text.len())..]
                .find('\n')
                .map_or(text.len(), |n| span.start + n);
            let trailing = self
                .docs
                .iter()
                .find(|d| d.trailing && d.span.start >= span.end && d.span.start <= line_end)?;
            return Some(trailing.text.clone());
        }
        lines.reverse();
        Some(lines.join("\n"))
    }
}

/// Decodes and parses one source file. `bytes` may be anything.
pub fn parse_source(file: FileId, bytes: &[u8]) -> (String, Module) {
    let mut diagnostics = Vec::new();
    if bytes.len() > MAX_SOURCE_BYTES {
        diagnostics.push(
            Diagnostic::error(
                Code::FileTooLarge,
                format!(
                    "source file is {} bytes; the limit is {MAX_SOURCE_BYTES}",
                    bytes.len()
                ),
            )
            .at(file, Span::new(0, 0), "file starts here")
            .hint("split the spec into modules with `import`"),
        );
        return (
            String::new(),
            Module {
                file,
                items: Vec::new(),
                docs: Vec::new(),
                diagnostics,
                broken: Vec::new(),
            },
        );
    }
    if let Some(nul) = bytes.iter().position(|b| *b == 0) {
        let text = String::from_utf8_lossy(bytes).into_owned();
        diagnostics.push(
            Diagnostic::error(Code::BinaryFile, "this is a binary file, not a .hnn spec")
                .at(file, Span::new(nul, nul + 1), "NUL byte here")
                .hint("pass the .hnn text file; network weight files go in `network` items"),
        );
        return (
            text,
            Module {
                file,
                items: Vec::new(),
                docs: Vec::new(),
                diagnostics,
                broken: Vec::new(),
            },
        );
    }
    let text = match std::str::from_utf8(bytes) {
        Ok(t) => t.to_string(),
        Err(e) => {
            let at = e.valid_up_to();
            let text = String::from_utf8_lossy(bytes).into_owned();
            diagnostics.push(
                Diagnostic::error(Code::InvalidUtf8, "source file is not valid UTF-8")
                    .at(file, Span::new(at, at + 1), "invalid byte here")
                    .hint("save the file as UTF-8"),
            );
            return (
                text,
                Module {
                    file,
                    items: Vec::new(),
                    docs: Vec::new(),
                    diagnostics,
                    broken: Vec::new(),
                },
            );
        }
    };
    let module = parse_text(file, &text);
    (text, module)
}

/// Parses text: items that parse are kept, each failing item gives one diagnostic.
pub fn parse_text(file: FileId, text: &str) -> Module {
    let split = split::split(file, text);
    let mut diagnostics = split.diagnostics;
    let mut items = Vec::new();
    let mut broken = Vec::new();
    for chunk in &split.chunks {
        let body = &text[chunk.span.start..chunk.span.end];
        let parsed = if chunk.skip {
            None
        } else {
            parser::parse_item(file, body, chunk.span.start, &chunk.owner, &mut diagnostics)
        };
        match parsed {
            Some(item) => items.push(item),
            None => broken.extend(chunk.owner.split_whitespace().nth(1).map(str::to_string)),
        }
    }
    diagnostics.sort_by_key(|d| d.primary.as_ref().map(|l| l.span.start));
    Module {
        file,
        items,
        docs: split.docs,
        diagnostics,
        broken,
    }
}
