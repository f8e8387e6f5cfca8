//! A fast lexical pass before the parser: it cuts the file into top-level items, checks
//! delimiters and nesting, and collects doc comments.
//!
//! Why: pest stops at the first error, so each item is parsed on its own and one bad
//! item never hides the errors of the next. Checking nesting here also bounds the
//! parser's recursion, whatever the input.

use crate::diag::{Code, Diagnostic, FileId, Span};

/// Deepest bracket nesting accepted (`(`, `[`, `{` together).
pub const MAX_NESTING: usize = 64;
/// Longest run of operators with no operand between them (`- - - x`).
/// Most conditional expressions (`then`) in one item: each may nest inside the last
/// without a bracket, so this bounds the parser's recursion as [`MAX_NESTING`] does.
pub const MAX_CONDITIONALS: usize = 64;
/// Most `if` in one item (rules and conditionals): a run of `if` without `then` nests
/// too before it fails to parse.
pub const MAX_IFS: usize = 256;
pub const MAX_OPERATOR_RUN: usize = 16;
/// Most `^` in one item (each one is a level of right-nested power).
pub const MAX_POWERS: usize = 256;

/// Words that start a top-level item. They are reserved and no member starts with one,
/// so they cut the file even inside an unclosed item (that is how recovery works).
pub const ITEM_KEYWORDS: &[&str] = &["import", "const", "system", "network", "planner", "scenario", "verify", "train"];

/// One top-level item's text range, or a stretch of text that belongs to no item.
#[derive(Debug, Clone)]
pub struct Chunk {
    pub span: Span,
    /// `system Cart`: the item keyword and name, for messages (empty before the first item).
    pub owner: String,
    /// Set when a delimiter or nesting problem was already reported: the parser
    /// would only repeat it in worse words.
    pub skip: bool,
}

/// A `///` comment: its text (without the slashes) and whether code stands before it
/// on its line (then it documents that line's declaration).
#[derive(Debug, Clone, PartialEq)]
pub struct DocComment {
    pub span: Span,
    pub text: String,
    pub trailing: bool,
}

pub struct Split {
    pub chunks: Vec<Chunk>,
    pub docs: Vec<DocComment>,
    pub diagnostics: Vec<Diagnostic>,
}

struct Open {
    delim: u8,
    at: usize,
    /// The item keyword and name that own this delimiter, for messages.
    owner: String,
}

/// Cuts `text` into items. Runs in one pass over the bytes, with no recursion.
pub fn split(file: FileId, text: &str) -> Split {
    let bytes = text.as_bytes();
    let mut out = Split { chunks: Vec::new(), docs: Vec::new(), diagnostics: Vec::new() };
    let mut stack: Vec<Open> = Vec::new();
    let mut chunk_start = 0usize;
    let mut chunk_bad = false;
    let mut chunk_powers = 0usize;
    let mut chunk_thens = 0usize;
    let mut chunk_ifs = 0usize;
    let mut op_run = 0usize;
    let mut owner = String::new();
    let mut line_has_code = false;
    let mut i = 0usize;

    let mut has_code = false;
    // End of the last token that is neither whitespace nor a comment.
    let mut code_end = 0usize;
    let close_chunk = |out: &mut Split,
                       stack: &mut Vec<Open>,
                       start: usize,
                       end: usize,
                       bad: bool,
                       owner: &str,
                       has_code: bool,
                       code_end: usize| {
        let mut skip = bad;
        if let Some(open) = stack.last() {
            let closer = closer_of(open.delim);
            // Point just after the item's last code (not a trailing comment, not the
            // next item).
            let end = code_end.max(start).min(end);
            out.diagnostics.push(
                Diagnostic::error(
                    Code::Unclosed,
                    format!("expected `{closer}` to close `{}` opened at {}", open.owner, line_col(text, open.at)),
                )
                .at(file, Span::new(end, end), format!("`{closer}` expected here"))
                .also(file, Span::new(open.at, open.at + 1), "opened here")
                .hint(format!("add `{closer}` at the end of `{}`", open.owner)),
            );
            skip = true;
        }
        stack.clear();
        if has_code {
            out.chunks.push(Chunk { span: Span::new(start, end), owner: owner.to_string(), skip });
        }
    };

    while i < bytes.len() {
        let b = bytes[i];
        let comment = b == b'/' && matches!(bytes.get(i + 1), Some(&b'/') | Some(&b'*'));
        let is_code = !(comment || matches!(b, b'\n' | b' ' | b'\t' | b'\r'));
        match b {
            b'\n' => {
                line_has_code = false;
                i += 1;
            }
            b' ' | b'\t' | b'\r' => i += 1,
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                let end = text[i..].find('\n').map_or(bytes.len(), |n| i + n);
                let is_doc = bytes.get(i + 2) == Some(&b'/') && bytes.get(i + 3) != Some(&b'/');
                if is_doc {
                    out.docs.push(DocComment {
                        span: Span::new(i, end),
                        text: text[i + 3..end].trim().to_string(),
                        trailing: line_has_code,
                    });
                }
                i = end;
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => match text[i + 2..].find("*/") {
                Some(n) => i = i + 2 + n + 2,
                None => {
                    out.diagnostics.push(
                        Diagnostic::error(Code::UnterminatedComment, "block comment is never closed")
                            .at(file, Span::new(i, i + 2), "comment opened here")
                            .hint("close it with `*/`"),
                    );
                    chunk_bad = true;
                    i = bytes.len();
                }
            },
            b'"' => {
                line_has_code = true;
                has_code = true;
                let end = text[i + 1..].find(['"', '\n']).map_or(bytes.len(), |n| i + 1 + n);
                i = if bytes.get(end) == Some(&b'"') { end + 1 } else { end };
                op_run = 0;
            }
            b'(' | b'[' | b'{' => {
                line_has_code = true;
                has_code = true;
                stack.push(Open { delim: b, at: i, owner: owner.clone() });
                if stack.len() > MAX_NESTING && !chunk_bad {
                    out.diagnostics.push(
                        Diagnostic::error(Code::TooDeep, format!("brackets nested more than {MAX_NESTING} deep"))
                            .at(file, Span::new(i, i + 1), "too deep here")
                            .hint("split the expression using `const` items"),
                    );
                    chunk_bad = true;
                }
                op_run = 0;
                i += 1;
            }
            b')' | b']' | b'}' => {
                line_has_code = true;
                has_code = true;
                match stack.pop() {
                    Some(open) if closer_of(open.delim) == b as char => {}
                    Some(open) => {
                        out.diagnostics.push(
                            Diagnostic::error(
                                Code::Unmatched,
                                format!(
                                    "`{}` does not match `{}` opened at {}",
                                    b as char,
                                    open.delim as char,
                                    line_col(text, open.at)
                                ),
                            )
                            .at(file, Span::new(i, i + 1), "mismatched delimiter")
                            .also(file, Span::new(open.at, open.at + 1), "opened here")
                            .hint(format!("close it with `{}`", closer_of(open.delim))),
                        );
                        chunk_bad = true;
                    }
                    None => {
                        out.diagnostics.push(
                            Diagnostic::error(Code::Unmatched, format!("unmatched `{}`", b as char))
                                .at(file, Span::new(i, i + 1), "nothing to close here")
                                .hint("remove it, or add the opening delimiter it belongs to"),
                        );
                        chunk_bad = true;
                    }
                }
                op_run = 0;
                i += 1;
            }
            b'+' | b'-' | b'*' | b'/' | b'^' => {
                line_has_code = true;
                has_code = true;
                op_run += 1;
                if b == b'^' {
                    chunk_powers += 1;
                }
                if (op_run > MAX_OPERATOR_RUN || chunk_powers == MAX_POWERS + 1) && !chunk_bad {
                    out.diagnostics.push(
                        Diagnostic::error(Code::TooDeep, "expression has too many nested operators")
                            .at(file, Span::new(i, i + 1), "here")
                            .hint(format!(
                                "at most {MAX_OPERATOR_RUN} operators in a row and {MAX_POWERS} `^` per item"
                            )),
                    );
                    chunk_bad = true;
                }
                i += 1;
            }
            _ if b.is_ascii_alphabetic() || b == b'_' => {
                line_has_code = true;
                let start = i;
                while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                    i += 1;
                }
                let word = &text[start..i];
                if ITEM_KEYWORDS.contains(&word) {
                    close_chunk(&mut out, &mut stack, chunk_start, start, chunk_bad, &owner, has_code, code_end);
                    chunk_start = start;
                    chunk_bad = false;
                    chunk_powers = 0;
                    chunk_thens = 0;
                    chunk_ifs = 0;
                    owner = format!("{word} {}", next_word(text, i));
                    owner = owner.trim_end().to_string();
                }
                if word == "if" || word == "elseif" {
                    chunk_ifs += 1;
                    if chunk_ifs == MAX_IFS + 1 && !chunk_bad {
                        out.diagnostics.push(
                            Diagnostic::error(Code::TooDeep, format!("more than {MAX_IFS} `if` in one item"))
                                .at(file, Span::new(start, i), "one too many")
                                .hint("split the item: a planner rarely needs that many rules or conditions"),
                        );
                        chunk_bad = true;
                    }
                }
                if word == "then" || word == "elseif" {
                    chunk_thens += 1;
                    if chunk_thens == MAX_CONDITIONALS + 1 && !chunk_bad {
                        out.diagnostics.push(
                            Diagnostic::error(
                                Code::TooDeep,
                                format!("more than {MAX_CONDITIONALS} conditional branches in one item"),
                            )
                            .at(file, Span::new(start, i), "one too many")
                            .hint("split the item, or name repeated parts with `const` items"),
                        );
                        chunk_bad = true;
                    }
                }
                has_code = true;
                op_run = 0;
            }
            _ => {
                line_has_code = true;
                has_code = true;
                op_run = 0;
                // Step over a whole UTF-8 character.
                i += text[i..].chars().next().map_or(1, char::len_utf8);
            }
        }
        if is_code {
            code_end = i;
        }
    }
    close_chunk(&mut out, &mut stack, chunk_start, bytes.len(), chunk_bad, &owner, has_code, code_end);
    out
}

/// The end of the last token of `text` that is neither whitespace nor a comment (0 when
/// there is none).
pub fn code_end(text: &str) -> usize {
    let bytes = text.as_bytes();
    let (mut i, mut end) = (0usize, 0usize);
    while i < bytes.len() {
        match bytes[i] {
            b' ' | b'\t' | b'\r' | b'\n' => i += 1,
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                i = text[i..].find('\n').map_or(bytes.len(), |n| i + n);
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                i = text[i + 2..].find("*/").map_or(bytes.len(), |n| i + 2 + n + 2);
            }
            b'"' => {
                let close = text[i + 1..].find(['"', '\n']).map_or(bytes.len(), |n| i + 1 + n);
                i = if bytes.get(close) == Some(&b'"') { close + 1 } else { close };
                end = i;
            }
            _ => {
                i += text[i..].chars().next().map_or(1, char::len_utf8);
                end = i;
            }
        }
    }
    end
}

/// Whether `text` holds only whitespace and comments.
pub fn is_blank(text: &str) -> bool {
    code_end(text) == 0
}

fn next_word(text: &str, from: usize) -> &str {
    let rest = text[from..].trim_start_matches([' ', '\t']);
    let end = rest.find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == '.')).unwrap_or(rest.len());
    &rest[..end]
}

fn closer_of(open: u8) -> char {
    match open {
        b'(' => ')',
        b'[' => ']',
        _ => '}',
    }
}

fn line_col(text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    format!("{line}:{col}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cut(text: &str) -> Vec<&str> {
        split(FileId(0), text).chunks.iter().map(|c| &text[c.span.start..c.span.end]).collect()
    }

    #[test]
    fn cuts_at_item_keywords() {
        let text = "system A { state x }\n/// doc\nnetwork n = \"a.json\"\nverify P on S";
        let chunks = cut(text);
        assert_eq!(chunks.len(), 3);
        assert!(chunks[0].starts_with("system A"));
        assert!(chunks[1].starts_with("network n"));
    }

    #[test]
    fn reports_unclosed_brace_with_owner() {
        let s = split(FileId(0), "system Cart {\n state x\nnetwork n = \"a\"");
        assert_eq!(s.diagnostics.len(), 1);
        assert_eq!(s.diagnostics[0].message, "expected `}` to close `system Cart` opened at 1:13");
        assert_eq!(s.chunks.len(), 2);
        assert!(s.chunks[0].skip && !s.chunks[1].skip);
    }

    #[test]
    fn unclosed_brace_points_after_the_last_code() {
        let text = "system Cart {\n der x = v   // trailing\n\nnetwork n = \"a\"";
        let s = split(FileId(0), text);
        let at = s.diagnostics[0].primary.as_ref().map(|l| l.span.start);
        assert_eq!(at, text.find("v   //").map(|i| i + 1));
    }

    #[test]
    fn code_end_skips_comments_and_whitespace() {
        assert_eq!(code_end("const k = // todo\n/* later */\n"), 9);
        assert_eq!(code_end("x = \"a // b\"  "), 12);
        assert!(is_blank("  // only\n/* comments */\n"));
        assert!(!is_blank("/* c */ x"));
    }

    #[test]
    fn deep_nesting_is_bounded() {
        let text = format!("const c = {}1{}", "(".repeat(20_000), ")".repeat(20_000));
        let s = split(FileId(0), &text);
        assert_eq!(s.diagnostics.len(), 1);
        assert_eq!(s.diagnostics[0].code, Code::TooDeep);
        assert!(s.chunks[0].skip);
    }

    #[test]
    fn runs_of_if_are_bounded() {
        // `if if if ...` nests in the grammar even without `then`
        let text = format!("planner P for S {{ every 1 s; u = {}x }}", "if ".repeat(20_000));
        let s = split(FileId(0), &text);
        assert_eq!(s.diagnostics.len(), 1);
        assert_eq!(s.diagnostics[0].code, Code::TooDeep);
        assert!(s.chunks[0].skip);
    }

    #[test]
    fn collects_doc_comments() {
        let s = split(FileId(0), "/// leading\nsystem A {\n state x /// trailing\n}");
        assert_eq!(s.docs.len(), 2);
        assert!(!s.docs[0].trailing && s.docs[1].trailing);
        assert_eq!(s.docs[1].text, "trailing");
    }

    #[test]
    fn keywords_in_strings_and_comments_do_not_cut() {
        assert_eq!(cut("network n = \"system.json\" // verify this\n/* train */").len(), 1);
    }
}
