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
    "during",
    "then",
    "elseif",
    "else",
    "disturbance",
    "noise",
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
        for d in self.docs.iter().rev().filter(|d| !d.trailing && d.span.end <= span.start) {
            let between = text.get(d.span.end..cursor).unwrap_or("x");
            if !between.trim().is_empty() {
                break;
            }
            lines.push(&d.text);
            cursor = d.span.start;
        }
        if lines.is_empty() {
            let line_end = text[span.start.min(text.len())..].find('\n').map_or(text.len(), |n| span.start + n);
            let trailing =
                self.docs.iter().find(|d| d.trailing && d.span.start >= span.end && d.span.start <= line_end)?;
            return Some(trailing.text.clone());
        }
        lines.reverse();
        Some(lines.join("\n"))
    }
}

/// The text that diagnostics show for a source file; every span [`parse_source`] reports
/// indexes it. A file over the size limit shows nothing; a binary file shows only what
/// comes before its first NUL byte, which shows as U+FFFD (a binary file may have no
/// line breaks at all); invalid UTF-8 shows as U+FFFD, up to the end of the line of the
/// first invalid byte.
pub fn source_text(bytes: &[u8]) -> String {
    if bytes.len() > MAX_SOURCE_BYTES {
        return String::new();
    }
    if let Some(nul) = bytes.iter().position(|b| *b == 0) {
        let mut text: String = String::from_utf8_lossy(&bytes[..nul])
            .chars()
            .map(|c| if c.is_control() && c != '\n' && c != '\t' { char::REPLACEMENT_CHARACTER } else { c })
            .collect();
        text.push(char::REPLACEMENT_CHARACTER);
        return text;
    }
    match std::str::from_utf8(bytes) {
        Ok(t) => t.to_string(),
        Err(e) => {
            let lossy = String::from_utf8_lossy(bytes);
            let at = e.valid_up_to();
            let end = lossy.get(at..).and_then(|rest| rest.find('\n')).map_or(lossy.len(), |n| at + n);
            lossy.get(..end).unwrap_or_default().to_string()
        }
    }
}

/// Decodes and parses one source file. `bytes` may be anything.
pub fn parse_source(file: FileId, bytes: &[u8]) -> (String, Module) {
    let mut diagnostics = Vec::new();
    if bytes.len() > MAX_SOURCE_BYTES {
        diagnostics.push(
            Diagnostic::error(
                Code::FileTooLarge,
                format!("source file is {} bytes; the limit is {MAX_SOURCE_BYTES}", bytes.len()),
            )
            .at(file, Span::new(0, 0), "file starts here")
            .hint("split the spec into modules with `import`"),
        );
        return (String::new(), Module { file, items: Vec::new(), docs: Vec::new(), diagnostics, broken: Vec::new() });
    }
    if bytes.contains(&0) {
        // The text shown ends with the NUL byte, as U+FFFD.
        let text = source_text(bytes);
        let nul = text.len() - char::REPLACEMENT_CHARACTER.len_utf8();
        let mut d = Diagnostic::error(Code::BinaryFile, "this is a binary file, not a .hnn spec").at(
            file,
            Span::new(nul, text.len()),
            "NUL byte here",
        );
        d = if looks_like_utf16(bytes) {
            d.hint("the file looks like UTF-16 text: save it as UTF-8")
        } else {
            d.hint("pass the .hnn text file; network weight files go in `network` items")
        };
        diagnostics.push(d);
        return (text, Module { file, items: Vec::new(), docs: Vec::new(), diagnostics, broken: Vec::new() });
    }
    let text = match std::str::from_utf8(bytes) {
        Ok(t) => t.to_string(),
        Err(e) => {
            let at = e.valid_up_to();
            let text = source_text(bytes);
            // The lossy text shows the bad byte as U+FFFD, three bytes long.
            let width = char::REPLACEMENT_CHARACTER.len_utf8();
            diagnostics.push(
                Diagnostic::error(Code::InvalidUtf8, "source file is not valid UTF-8")
                    .at(file, Span::new(at, at + width), "invalid byte here")
                    .hint("save the file as UTF-8"),
            );
            return (text, Module { file, items: Vec::new(), docs: Vec::new(), diagnostics, broken: Vec::new() });
        }
    };
    let module = parse_text(file, &text);
    (text, module)
}

/// A byte-order mark of UTF-16, or NUL in every other byte of the start (ASCII text
/// saved as UTF-16).
fn looks_like_utf16(bytes: &[u8]) -> bool {
    if bytes.starts_with(&[0xFF, 0xFE]) || bytes.starts_with(&[0xFE, 0xFF]) {
        return true;
    }
    let head = &bytes[..bytes.len().min(64)];
    head.len() >= 4 && (head.iter().skip(1).step_by(2).all(|b| *b == 0) || head.iter().step_by(2).all(|b| *b == 0))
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
    Module { file, items, docs: split.docs, diagnostics, broken }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The did-you-mean list is every keyword of the grammar (its `k_*` rules), no more.
    #[test]
    fn keyword_words_are_the_grammars() {
        let mut grammar: Vec<&str> = include_str!("../../grammar/hnn.pest")
            .lines()
            .filter_map(|l| l.trim_start().strip_prefix("k_")?.split_once("= @{ \"")?.1.split('"').next())
            .collect();
        let mut ours = KEYWORD_WORDS.to_vec();
        grammar.sort_unstable();
        ours.sort_unstable();
        assert_eq!(ours, grammar);
    }

    fn one_error(text: &str) -> Diagnostic {
        let m = parse_text(FileId(0), text);
        assert_eq!(m.diagnostics.len(), 1, "{:?}", m.diagnostics);
        m.diagnostics[0].clone()
    }

    #[test]
    fn member_lists_replace_their_keywords_and_typos_get_a_hint() {
        let d = one_error("scenario S for A {\n    horizn 5 s\n}");
        assert!(d.message.contains("a scenario member (`initial`"), "{}", d.message);
        assert!(!d.message.contains("`horizon`, `window`, `initial`"), "{}", d.message);
        assert_eq!(d.hints, ["did you mean `horizon`?"]);
    }

    #[test]
    fn an_item_that_stops_short_is_reported_after_its_last_token() {
        let text = "const a = 1\nconst b =   // todo\n\nsystem S { state x; der x = 0 }";
        let d = one_error(text);
        let at = d.primary.map(|l| l.span.start);
        assert_eq!(at, text.find("=   //").map(|i| i + 1));
        assert!(d.message.ends_with("found the end of `const b`"), "{}", d.message);
    }

    #[test]
    fn spans_end_at_the_last_token() {
        let text = "system S {\n    state x\n    der x = 1   // trailing\n}";
        let m = parse_text(FileId(0), text);
        let Some(Item::System(s)) = m.items.first() else { panic!("no system: {:?}", m.diagnostics) };
        let Some(SysMember::Der { span, .. }) = s.members.get(1) else { panic!("no der") };
        assert_eq!(&text[span.start..span.end], "der x = 1");
    }

    #[test]
    fn binary_files_show_only_what_comes_before_the_nul() {
        let bytes = b"system A {}\n\x01\x00 and then a lot of binary";
        let (text, m) = parse_source(FileId(0), bytes);
        assert_eq!(text, source_text(bytes));
        assert_eq!(text, "system A {}\n\u{FFFD}\u{FFFD}");
        let span = m.diagnostics[0].primary.as_ref().map(|l| l.span);
        assert_eq!(span, Some(Span::new(15, 18)));
    }
}
