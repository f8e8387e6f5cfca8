//! A forgiving lexer for the editor features: words, numbers, units, strings, comments and
//! punctuation with byte spans. It never fails: the text being typed is rarely a valid
//! spec, and completion and highlighting must still work on it.

use crate::diag::Span;
use std::sync::OnceLock;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tok {
    Word,
    Number,
    /// A unit after a number on its line, or after `:`.
    Unit,
    Str,
    Comment,
    /// One ASCII punctuation character, or a comparison operator (`<=`, `>=`, `==`).
    Punct,
}

#[derive(Debug, Clone, Copy)]
pub struct Token {
    pub kind: Tok,
    pub span: Span,
}

/// Every keyword word of the grammar, read from `grammar/hnn.pest` (its `k_*` rules), so
/// the editor features cannot drift from the parser.
pub fn keywords() -> &'static [String] {
    static WORDS: OnceLock<Vec<String>> = OnceLock::new();
    WORDS.get_or_init(|| {
        include_str!("../../grammar/hnn.pest")
            .lines()
            .filter_map(|l| {
                let rest = l.trim_start().strip_prefix("k_")?;
                let (_, rhs) = rest.split_once("= @{ \"")?;
                let word = rhs.split('"').next()?;
                Some(word.to_string())
            })
            .collect()
    })
}

pub fn is_keyword(word: &str) -> bool {
    keywords().iter().any(|k| k == word)
}

pub fn is_ident_char(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

/// A valid name: an identifier that is not a keyword.
pub fn is_name(word: &str) -> bool {
    let b = word.as_bytes();
    !b.is_empty() && !b[0].is_ascii_digit() && b.iter().all(|c| is_ident_char(*c)) && !is_keyword(word)
}

/// Whether a string or comment token runs to the end of its line or file (a line
/// comment, an unclosed block comment or string): a cursor at its end is still inside.
pub fn is_open(text: &str, t: &Token) -> bool {
    let s = text.get(t.span.start..t.span.end).unwrap_or("");
    match t.kind {
        Tok::Comment => s.starts_with("//") || s.len() < 4 || !s.ends_with("*/"),
        Tok::Str => s.len() < 2 || !s.ends_with('"'),
        _ => false,
    }
}

pub fn lex(text: &str) -> Vec<Token> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    let push = |out: &mut Vec<Token>, kind, start, end| out.push(Token { kind, span: Span::new(start, end) });
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c.is_ascii_whitespace() {
            i += 1;
        } else if c == b'/' && next == Some(b'/') {
            let end = text[i..].find('\n').map_or(b.len(), |n| i + n);
            push(&mut out, Tok::Comment, i, end);
            i = end;
        } else if c == b'/' && next == Some(b'*') {
            let end = text[i + 2..].find("*/").map_or(b.len(), |n| i + 2 + n + 2);
            push(&mut out, Tok::Comment, i, end);
            i = end;
        } else if c == b'"' {
            let body = i + 1 + b[i + 1..].iter().position(|x| *x == b'"' || *x == b'\n').unwrap_or(b.len() - i - 1);
            let end = if b.get(body) == Some(&b'"') { body + 1 } else { body };
            push(&mut out, Tok::Str, i, end);
            i = end;
        } else if c.is_ascii_digit() || (c == b'.' && next.is_some_and(|n| n.is_ascii_digit())) {
            let end = number_end(b, i);
            push(&mut out, Tok::Number, i, end);
            i = end;
            let j = skip(b, i, false);
            if let Some(u) = unit_end(b, j) {
                push(&mut out, Tok::Unit, j, u);
                i = u;
            }
        } else if c.is_ascii_alphabetic() || c == b'_' {
            let end = i + b[i..].iter().position(|x| !is_ident_char(*x)).unwrap_or(b.len() - i);
            push(&mut out, Tok::Word, i, end);
            i = end;
        } else if c == b':' {
            push(&mut out, Tok::Punct, i, i + 1);
            i += 1;
            let j = skip(b, i, true);
            if let Some(u) = unit_end(b, j) {
                push(&mut out, Tok::Unit, j, u);
                i = u;
            }
        } else if c.is_ascii() {
            let len = if matches!(c, b'<' | b'>' | b'=') && next == Some(b'=') { 2 } else { 1 };
            push(&mut out, Tok::Punct, i, i + len);
            i += len;
        } else {
            // Past a non-ASCII character: they only occur in comments and strings.
            i += text.get(i..).and_then(|r| r.chars().next()).map_or(1, char::len_utf8);
        }
    }
    out
}

/// Past spaces and tabs (and newlines too when `lines`).
fn skip(b: &[u8], mut i: usize, lines: bool) -> usize {
    while i < b.len() && (b[i] == b' ' || b[i] == b'\t' || (lines && b[i].is_ascii_whitespace())) {
        i += 1;
    }
    i
}

fn digits(b: &[u8], mut i: usize) -> usize {
    while i < b.len() && b[i].is_ascii_digit() {
        i += 1;
    }
    i
}

/// The grammar's `number`: `12`, `1.5`, `.5`, `2e-3`.
fn number_end(b: &[u8], i: usize) -> usize {
    let mut end = digits(b, i);
    if b.get(end) == Some(&b'.') {
        end = digits(b, end + 1);
    }
    if matches!(b.get(end), Some(b'e' | b'E')) {
        let mut j = end + 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        if digits(b, j) > j {
            end = digits(b, j);
        }
    }
    end
}

/// The grammar's `unit` starting at `i`: factors (`kg`, `rad`, `m`, `s`, `1`, with an
/// optional `^n`) joined by `*` or `/`, on one line.
fn unit_end(b: &[u8], i: usize) -> Option<usize> {
    let mut end = factor_end(b, i)?;
    loop {
        let j = skip(b, end, false);
        if !matches!(b.get(j), Some(b'*' | b'/')) || b.get(j + 1) == Some(&b'/') || b.get(j + 1) == Some(&b'*') {
            return Some(end);
        }
        match factor_end(b, skip(b, j + 1, false)) {
            Some(e) => end = e,
            None => return Some(end),
        }
    }
}

fn factor_end(b: &[u8], i: usize) -> Option<usize> {
    let atom = ["kg", "rad", "m", "s", "1"].iter().find(|a| {
        b.get(i..i + a.len()) == Some(a.as_bytes()) && !b.get(i + a.len()).is_some_and(|c| is_ident_char(*c))
    })?;
    let end = i + atom.len();
    let j = skip(b, end, false);
    if b.get(j) != Some(&b'^') {
        return Some(end);
    }
    let mut k = skip(b, j + 1, false);
    if b.get(k) == Some(&b'-') {
        k += 1;
    }
    let d = digits(b, k);
    Some(if d > k { d } else { end })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kinds(text: &str) -> Vec<(Tok, &str)> {
        lex(text).iter().map(|t| (t.kind, &text[t.span.start..t.span.end])).collect()
    }

    #[test]
    fn units_follow_numbers_and_colons_only() {
        let k = kinds("state v: m/s^2 // c\nx = 2 m/s * mode + 3\nm");
        assert!(k.contains(&(Tok::Unit, "m/s^2")));
        assert!(k.contains(&(Tok::Unit, "m/s")));
        assert!(k.contains(&(Tok::Word, "mode")));
        assert!(k.contains(&(Tok::Comment, "// c")));
        assert_eq!(k.last(), Some(&(Tok::Word, "m")));
    }

    #[test]
    fn never_fails_on_broken_text() {
        for text in ["\"open", "/* open", "1e", ".", "é\"x", "2 m^", "a: ", "\u{0}"] {
            let _ = lex(text);
        }
        assert_eq!(kinds("\"open"), [(Tok::Str, "\"open")]);
    }

    #[test]
    fn grammar_keywords_include_conditionals() {
        for w in ["import", "then", "elseif", "else", "during", "disturbance"] {
            assert!(is_keyword(w), "{w}");
        }
        assert!(is_name("x_1") && !is_name("then") && !is_name("1x") && !is_name(""));
    }
}
